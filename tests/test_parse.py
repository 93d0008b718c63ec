"""The parser: every construct gives the right syntax-tree shape with positions; syntax errors
give the exact line and column and a useful hint."""
from __future__ import annotations

import pytest
from frontend_helpers import BIPED, at, dedent, one_error, where

from esm.base.errors import SpecError
from esm.lang import syntax as S
from esm.lang.parse import parse


def machine(src: str, name: str | None = None) -> S.EsmDecl:
    spec = parse(src, "t.esm")
    return spec.machines[0] if name is None else next(m for m in spec.machines if m.name == name)


def actions_of(body: str, data: str = "") -> tuple[str, list]:
    src = dedent("""
        esm A {
          activity x : {S, T} = S
        %s  channels c, d
          events e, f
          actions {
        %s
          }
        }
    """) % (data, body)
    return src, machine(src).actions


# ---------------------------------------------------------------- whole files


def test_biped_shape():
    spec = parse(BIPED, "biped.esm")
    assert spec.filename == "biped.esm" and spec.source == BIPED
    assert [m.name for m in spec.machines] == ["P_E", "P_D", "CONTROLADOR"]
    c = spec.machines[2]
    assert where(c) == at(BIPED, "esm CONTROLADOR")
    assert c.name_pos.line, c.name_pos.column == at(BIPED, "CONTROLADOR")
    assert [a.kind for a in c.activities] == ["activity"]
    assert c.activities[0].name == "x_C"
    assert [v.name.ident for v in c.data] == ["y_E", "y_D"]
    assert [n.ident for n in c.channels] == ["m_E", "m_D", "c_E", "c_D"]
    assert [n.ident for n in c.events] == ["alpha_E", "alpha_D"]
    assert len(c.actions) == 6 and c.actions_blocks == 1
    (system,) = spec.systems
    assert system.name == "Biped" and [p.name for p in system.parts] == ["P_E", "P_D", "CONTROLADOR"]
    assert where(system.parts[2]) == at(BIPED, "CONTROLADOR", 1)
    (prop,) = spec.properties
    assert prop.name == "never_both_in_transfer"
    assert prop.text == "always not (x_E = T_E and x_D = T_D)"
    assert isinstance(prop.formula, S.Temporal) and prop.formula.op == "always"
    assert where(prop) == at(BIPED, "property")


def test_activity_declaration_shape_and_positions():
    src = "esm M {\n  activity x : {A, B, C} = B\n}\n"
    m = machine(src)
    (act,) = m.activities
    assert act.kind == "activity" and act.name == "x"
    assert isinstance(act.type, S.EnumTypeExpr)
    assert [v.ident for v in act.type.values] == ["A", "B", "C"]
    assert where(act) == (2, 3)
    assert where(act.type) == at(src, "{A")
    assert where(act.type.values[2]) == at(src, "C}")
    assert isinstance(act.init, S.Qualified) and act.init.name.ident == "B"
    assert where(act.init) == at(src, "B\n")
    assert act.pos.end_line == 2 and act.pos.end_column == len("  activity x : {A, B, C} = B") + 1


# ---------------------------------------------------------------- types


@pytest.mark.parametrize("text, kind", [
    ("{V1, V2}", S.EnumTypeExpr),
    ("0..7", S.RangeTypeExpr),
    ("-3..N", S.RangeTypeExpr),
    ("bool", S.BoolTypeExpr),
    ("type(P.x)", S.TypeOf),
    ("Phase", S.NamedType),
])
def test_types(text, kind):
    src = f"esm M {{\n  activity x : {{A}} = A\n  data y : {text}\n}}\n"
    (y,) = machine(src).data
    assert isinstance(y.type, kind)
    assert where(y.type) == at(src, text)
    assert y.init is None  # no initial value written
    assert y.pos.end_column == at(src, text)[1] + len(text)


def test_type_details():
    src = dedent("""
        const N = 4
        type Phase = {S, T}
        esm M {
          activity x : Phase = S
          data r : -1..N + 1 = 0
          data t : type(Q.v) = T
          data b : bool = TRUE
          data f : bool = false
        }
    """)
    spec = parse(src)
    (c,) = spec.consts
    assert c.name == "N" and isinstance(c.value, S.IntLit) and c.value.value == 4 and where(c) == (1, 1)
    (t,) = spec.types
    assert t.name == "Phase" and isinstance(t.type, S.EnumTypeExpr) and where(t) == (2, 1)
    m = spec.machines[0]
    assert isinstance(m.activities[0].type, S.NamedType) and m.activities[0].type.name == "Phase"
    r, tv, b, f = m.data
    rng = r.type.range
    assert isinstance(rng.lo, S.UnaryOp) and rng.lo.op == "neg" and rng.lo.arg.value == 1
    assert isinstance(rng.hi, S.BinaryOp) and rng.hi.op == "+"
    assert isinstance(r.init, S.IntLit) and r.init.value == 0
    q = tv.type.var
    assert q.machine.ident == "Q" and q.name.ident == "v"
    assert where(q.name) == at(src, "v)")
    assert isinstance(b.init, S.BoolLit) and b.init.value is True
    assert isinstance(f.init, S.BoolLit) and f.init.value is False


def test_indexed_declarations():
    src = "esm M {\n  activity x : {V[0..3], W} = V[0]\n  data y[0..2] : bool\n  channels c[1], d[0..2]\n}\n"
    m = machine(src)
    vals = m.activities[0].type.values
    assert vals[0].ident == "V" and isinstance(vals[0].indexes[0], S.Range)
    assert vals[1].ident == "W" and vals[1].indexes == []
    init = m.activities[0].init
    assert init.name.ident == "V" and init.name.indexes[0].value == 0
    (y,) = m.data
    assert isinstance(y.name, S.Name) and y.name.ident == "y" and isinstance(y.name.indexes[0], S.Range)
    c, d = m.channels
    assert c.indexes[0].value == 1 and isinstance(d.indexes[0], S.Range)
    assert where(d) == at(src, "d[")


# ---------------------------------------------------------------- actions: arrow form


def test_arrow_forms():
    src, acts = actions_of("""\
    S -> T
    S -> T :
    T -> S : e
    S -> S : [y = 1]
    S -> T : [y < 2 or not b] f[y : y + 1, b : TRUE]
    T -> T : c!y + 1
    T -> S : d?y
    T -> T : c!e""", "  data y : 0..3 = 0\n  data b : bool = false\n")
    assert [a.form for a in acts] == ["arrow"] * 8
    a0, a1, a2, a3, a4, a5, a6, a7 = acts
    assert (a0.source.ident, a0.dest.ident, a0.guard, a0.operation) == ("S", "T", None, None)
    assert where(a0) == at(src, "S -> T") and where(a0.dest) == at(src, "T\n")
    assert a1.guard is None and a1.operation is None
    assert a2.operation.kind == "event" and a2.operation.label.ident == "e" and a2.guard is None
    assert a3.operation is None and isinstance(a3.guard, S.BinaryOp) and a3.guard.op == "="
    assert a3.guard_text == "y = 1" and a3.op_text == ""
    assert where(a3.guard) == at(src, "y = 1")
    # guard + assignment with two parallel assignments
    g = a4.guard
    assert g.op == "or" and g.right.op == "not"
    op = a4.operation
    assert op.kind == "assign" and op.label.ident == "f"
    assert [t.ident for t, _, _ in op.assignments] == ["y", "b"]
    assert op.assignments[0][1].op == "+" and op.assignments[1][1].value is True
    assert op.assignments[1][2].line == at(src, "b : TRUE")[0]
    assert where(op.assignments[1][0]) == at(src, "b : TRUE")
    assert a4.op_text == "f[y : y + 1, b : TRUE]"
    assert a4.text == "S -> T : [y < 2 or not b] f[y : y + 1, b : TRUE]"
    # send of a term, receive into a variable, send of an event
    assert a5.operation.kind == "send" and a5.operation.channel.ident == "c"
    assert a5.operation.message.op == "+"
    assert where(a5.operation) == at(src, "c!y")
    assert a6.operation.kind == "receive" and a6.operation.target.ident == "y"
    assert a6.operation.channel.ident == "d"
    assert a7.operation.kind == "send" and a7.operation.message.name.ident == "e"


def test_semicolons_and_newlines_separate_actions():
    _, acts = actions_of("    S -> T : e; T -> S : f;\n    S -> S\n\n\n    T -> T;")
    assert [(a.source.ident, a.dest.ident) for a in acts] == [("S", "T"), ("T", "S"), ("S", "S"), ("T", "T")]


def test_guard_may_span_lines_inside_brackets():
    src, acts = actions_of("    S -> T : [x = S and\n              x = S] e\n    T -> S")
    assert len(acts) == 2 and acts[0].guard.op == "and" and acts[0].operation.label.ident == "e"
    assert acts[0].guard_text == "x = S and x = S"


def test_comments():
    src = dedent("""
        # a comment
        // another
        esm A {   # after a brace
          activity x : {S} = S   // after a declaration
          actions {
            S -> S   # trailing
            // a whole line
            S -> S   // trailing too
          }
        }  # end
    """)
    m = machine(src)
    assert len(m.actions) == 2
    assert where(m) == (3, 1)
    assert where(m.actions[1]) == at(src, "S -> S", 1)


def test_multiple_actions_blocks_are_joined():
    src = "esm A {\n activity x : {S} = S\n actions { S -> S }\n actions { S -> S\n S -> S }\n}\n"
    m = machine(src)
    assert m.actions_blocks == 2 and len(m.actions) == 3


# ---------------------------------------------------------------- actions: the paper's quadruple form


def test_quadruple_forms():
    src, acts = actions_of("""\
    (T, e, -, S)
    (S, c?f, -, T)
    (S, TRUE, c!x, S)
    (T, y = 1, d!e, S)
    (S, y = 1, ∅, T)
    (S, c?y, ∅, T)
    (T, TRUE, f[y : 0], T)
    (x, (T, e, -, S))""", "  data y : 0..3 = 0\n")
    assert [a.form for a in acts] == ["quad"] * 8
    ev, rcv, snd, gsnd, empty, rcv2, asg, wrapped = acts
    # an event label in the guard slot stays a name; the resolver decides it is the event
    assert isinstance(ev.guard, S.Qualified) and ev.guard.name.ident == "e"
    assert ev.operation is None and ev.guard_slot_op is None
    assert (ev.source.ident, ev.dest.ident) == ("T", "S")
    assert where(ev.guard) == at(src, "e, -")
    # a receive in the guard slot is the operation
    assert rcv.guard is None and rcv.operation is None
    assert rcv.guard_slot_op.kind == "receive" and rcv.guard_slot_op.channel.ident == "c"
    assert rcv.guard_slot_op.target.ident == "f"
    assert where(rcv.guard_slot_op) == at(src, "c?f")
    assert isinstance(snd.guard, S.BoolLit) and snd.operation.kind == "send"
    assert snd.operation.message.name.ident == "x"
    assert gsnd.guard.op == "=" and gsnd.operation.kind == "send"
    assert gsnd.guard_text == "y = 1" and gsnd.op_text == "d!e"
    assert empty.operation is None and empty.guard.op == "="  # ∅ is the empty operation
    assert rcv2.guard_slot_op.kind == "receive" and rcv2.guard_slot_op.target.ident == "y"
    assert asg.operation.kind == "assign"
    # the paper's fuller form (variable, (quadruple))
    assert (wrapped.source.ident, wrapped.dest.ident) == ("T", "S")
    assert wrapped.guard.name.ident == "e"
    assert where(wrapped) == at(src, "(x, (T")
    assert wrapped.text == "(x, (T, e, -, S))"


def test_send_in_the_guard_slot_is_accepted():
    _, acts = actions_of("    (S, c!e, -, T)")
    (a,) = acts
    assert a.guard_slot_op.kind == "send" and a.guard_slot_op.channel.ident == "c"


def test_paper_biped_parses_like_arrow_biped():
    arrow = parse(BIPED)
    quad_src = BIPED.replace("T_E -> S_E : beta_E", "(T_E, beta_E, -, S_E)").replace(
        "S_E -> T_E : c_E?alpha_E", "(x_E, (S_E, c_E?alpha_E, ∅, T_E))").replace(
        "L2 -> L3 : [y_E = S_E] c_D!alpha_D", "(L2, y_E = S_E, c_D!alpha_D, L3)")
    quad = parse(quad_src)
    assert [len(m.actions) for m in quad.machines] == [len(m.actions) for m in arrow.machines]
    assert [a.form for a in quad.machines[0].actions] == ["quad", "quad", "arrow", "arrow"]


# ---------------------------------------------------------------- families and loops


def test_family_and_for():
    src = dedent("""
        const N = 5
        esm Leg[i : 0..N] {
          activity x : {S, T} = S
          channels c[i], c[(i + 1) % 6]
          events lift[i]
          actions {
            S -> T : c[i]?lift[i]
            for j in 0..5 {
              T -> T : [j = i] c[(i + 1) % 6]!lift[i]
              for k in 0..1 { S -> S }
            }
          }
        }
    """)
    m = machine(src)
    (p,) = m.params
    assert p.name == "i" and isinstance(p.range, S.Range) and p.range.hi.name.ident == "N"
    assert where(p) == at(src, "i : 0..N")
    assert m.channels[1].indexes[0].op == "%"
    recv, loop = m.actions
    assert recv.operation.target.ident == "lift" and recv.operation.target.indexes[0].name.ident == "i"
    assert isinstance(loop, S.ForActions) and loop.var == "j"
    assert (loop.range.lo.value, loop.range.hi.value) == (0, 5)
    assert where(loop) == at(src, "for j")
    send, inner = loop.body
    assert send.operation.kind == "send" and send.operation.channel.indexes[0].op == "%"
    assert isinstance(inner, S.ForActions) and inner.var == "k" and len(inner.body) == 1


def test_two_family_parameters():
    m = machine("esm G[i : 0..1, j : 0..2] { activity x : {S} = S }")
    assert [p.name for p in m.params] == ["i", "j"]


# ---------------------------------------------------------------- systems


def test_systems():
    src = "esm A { activity x : {S} = S }\nesm L[i : 0..3] { activity x : {S} = S }\n" \
          "system One = A\nsystem Two = A || L[0] || L[1..3]\nsystem Three = L\n"
    spec = parse(src)
    one, two, three = spec.systems
    assert [p.name for p in one.parts] == ["A"]
    assert [(p.name, len(p.indexes)) for p in two.parts] == [("A", 0), ("L", 1), ("L", 1)]
    assert two.parts[1].indexes[0].value == 0 and isinstance(two.parts[2].indexes[0], S.Range)
    assert where(two.parts[2]) == at(src, "L[1..3]")
    assert where(two) == (4, 1)
    assert three.parts[0].indexes == []


# ---------------------------------------------------------------- properties


def prop(formula: str) -> S.PropertyDecl:
    src = f"esm A {{ activity x : {{S}} = S }}\nproperty p : {formula}\n"
    (p,) = parse(src).properties
    assert p.text == formula
    return p


def test_property_always_and_brackets():
    a = prop("always x = S").formula
    b = prop("[] x = S").formula
    assert a.op == b.op == "always"
    assert a.args[0].op == "=" and b.args[0].op == "="
    assert where(b) == (2, 14)


def test_property_never():
    f = prop("never (A@S and B.y > 2)").formula
    assert f.op == "never"
    inner = f.args[0]
    assert inner.op == "and"
    assert isinstance(inner.left, S.InActivity)
    assert inner.left.machine.ident == "A" and inner.left.activity.ident == "S"
    q = inner.right.left
    assert isinstance(q, S.Qualified) and q.machine.ident == "B" and q.name.ident == "y"


def test_property_in_activity_of_family_member():
    f = prop("always not (Leg[0]@T and Leg[1]@T)").formula
    left = f.args[0].arg.left
    assert isinstance(left, S.InActivity) and left.machine.ident == "Leg"
    assert left.machine.indexes[0].value == 0 and left.activity.ident == "T"
    assert where(left) == (2, 26)  # the L of Leg[0]


def test_property_count_forms():
    f = prop("always count(Leg, T) <= 3").formula.args[0]
    assert f.op == "<=" and isinstance(f.left, S.CountFamily)
    assert f.left.family == "Leg" and f.left.activity.ident == "T"
    g = prop("always count(i in 0..5 : Leg[i]@S) >= 3").formula.args[0]
    assert isinstance(g.left, S.Quantifier) and g.left.kind == "count" and g.left.var == "i"
    assert isinstance(g.left.body, S.InActivity)


def test_property_quantifiers_and_implication():
    f = prop("always forall i in 0..5 : Leg[i]@T -> Leg[(i + 1) % 6]@S").formula.args[0]
    assert isinstance(f, S.Quantifier) and f.kind == "forall" and f.var == "i"
    assert f.range.hi.value == 5
    assert f.body.op == "implies"
    e = prop("always exists j in 0..1 : Leg[j]@S").formula.args[0]
    assert e.kind == "exists"


def test_property_temporal_operators_parse():
    assert prop("eventually x = S").formula.op == "eventually"
    assert prop("<> x = S").formula.op == "eventually"
    assert prop("next x = S").formula.op == "next"
    u = prop("x = S until x = S").formula
    assert u.op == "until" and len(u.args) == 2
    nested = prop("always eventually x = S").formula
    assert nested.op == "always" and nested.args[0].op == "eventually"


@pytest.mark.parametrize("text, shape", [
    ("1 + 2 * 3 = 7", ("=", ("+", 1, ("*", 2, 3)), 7)),
    ("(1 + 2) * 3 = 9", ("=", ("*", ("+", 1, 2), 3), 9)),
    ("1 - 2 - 3 = -4", ("=", ("-", ("-", 1, 2), 3), ("neg", 4))),
    ("7 / 2 % 3 != 0", ("!=", ("%", ("/", 7, 2), 3), 0)),
    ("TRUE and FALSE or true", ("or", ("and", True, False), True)),
    ("not TRUE and FALSE", ("and", ("not", True), False)),
    ("TRUE -> FALSE -> TRUE", ("implies", True, ("implies", False, True))),
    ("1 < 2 and 2 <= 2 and 3 > 2 and 3 >= 3", ("and", ("and", ("and", ("<", 1, 2), ("<=", 2, 2)),
                                                        (">", 3, 2)), (">=", 3, 3))),
])
def test_expression_precedence(text, shape):
    def simplify(n):
        if isinstance(n, (S.IntLit, S.BoolLit)):
            return n.value
        if isinstance(n, S.UnaryOp):
            arg = simplify(n.arg)
            return ("neg", arg) if n.op == "neg" else ("not", arg)
        return (n.op, simplify(n.left), simplify(n.right))
    assert simplify(prop(f"always {text}").formula.args[0]) == shape


def test_keywords_are_reserved():
    d = one_error(parse, "esm A {\n  activity data : {S} = S\n}\n")
    assert (d.pos.line, d.pos.column) == (2, 12)
    assert "reserved" in d.message and "`data`" in d.message


def test_true_spellings():
    src = "esm A {\n activity x : {S} = S\n data b : bool = TRUE\n data c : bool = true\n}\n"
    b, c = machine(src).data
    assert b.init.value is True and c.init.value is True


# ---------------------------------------------------------------- syntax errors


GUARDED = "esm A {\n  activity x : {S} = S\n  data y : 0..1 = 0\n  actions {\n    S -> S : [%s]\n  }\n}\n"


def test_double_equals_hint():
    src = GUARDED % "y == 0"
    d = one_error(parse, src, "f.esm")
    assert d.filename == "f.esm"
    assert d.pos.line == 5 and d.pos.column in (at(src, "==")[1], at(src, "==")[1] + 1)
    assert d.hint == "equality is a single `=`"
    rendered = SpecError([d], src).render()
    assert rendered.startswith(f"f.esm:5:{d.pos.column}: error: ")
    assert "    S -> S : [y == 0]" in rendered and "^" in rendered


def test_double_ampersand_hint():
    src = GUARDED % "y = 0 && y = 1"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "&&")
    assert "and" in d.hint


def test_double_bar_hint():
    src = GUARDED % "y = 0 || y = 1"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "|| y")
    assert "or" in d.hint


def test_bang_negation_hint():
    src = GUARDED % "!(y = 0)"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "!(")
    assert "not" in d.hint and "!=" in d.hint


def test_missing_closing_brace_at_end_of_file():
    src = "esm A {\n  activity x : {S} = S\n  actions {\n    S -> S\n  }\n"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == (5, 4)  # just after the last character
    assert "ends" in d.message
    assert "`}`" in d.hint


def test_missing_comma_hint():
    src = "esm A {\n  activity x : {S T} = S\n}\n"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "T}")
    assert "`,` missing" in d.hint


def test_stray_semicolon_outside_actions():
    src = "esm A { activity x : {S} = S; }"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, ";")
    assert "`;`" in d.message


def test_unexpected_character():
    src = "esm A {\n  activity x : {S} = S $\n}\n"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "$")
    assert "'$'" in d.message


def test_in_activity_needs_a_machine():
    src = "esm A { activity x : {S} = S }\nproperty p : always A.x@S\n"
    d = one_error(parse, src)
    assert (d.pos.line, d.pos.column) == at(src, "A.x")
    assert "M@A" in d.hint


def test_two_operations_in_one_arrow_action_is_a_syntax_error():
    src = "esm A {\n activity x : {S} = S\n channels c\n events e\n actions {\n  S -> S : e c!e\n }\n}\n"
    d = one_error(parse, src)
    assert d.pos.line == 6 and d.pos.column == at(src, "c!e")[1]


def test_error_message_names_expected_tokens_in_plain_words():
    src = "esm A {\n  activity x : {S} = S\n  actions {\n    S -> \n  }\n}\n"
    d = one_error(parse, src)
    assert d.pos.line == 4
    assert "a name" in d.hint


def test_empty_and_comment_only_files():
    for src in ("", "   \n\n", "# only a comment\n// and another\n"):
        d = one_error(parse, src, "e.esm")
        assert "declares nothing" in d.message and (d.pos.line, d.pos.column) == (1, 1)
