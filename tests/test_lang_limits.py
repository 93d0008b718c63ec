"""The front end's limits and line counting (issue 7): small files that used to hang or end in an
internal error are refused at once, exit 2, with the position of what crossed the limit; layout
characters and old line endings do not shift positions."""
from __future__ import annotations

import pytest
from frontend_helpers import at, dedent
from hypothesis import given, settings
from hypothesis import strategies as st

import esm
from esm.base.errors import SpecError
from esm.cli import main
from esm.cli.exits import EXIT_INPUT
from esm.lang import limits
from esm.lang.parse import parse
from esm.lang.resolve import Resolver

MACHINE = dedent("""
    esm A {
      activity x : {S, T} = S
      data y : 0..3 = 0
      actions {
        S -> T
        T -> S
      }
    }
""")


def refused(src: str) -> tuple[str, object]:
    """The one error of `src` and the rendered report."""
    with pytest.raises(SpecError) as info:
        esm.loads(src, "bad.esm")
    errors = [d for d in info.value.diagnostics if d.severity == "error"]
    assert len(errors) == 1, [d.message for d in errors]
    return info.value.render(), errors[0]


def check_cli(capsys, tmp_path, src: str, name: str = "bad.esm") -> tuple[int, str]:
    path = tmp_path / name
    path.write_text(src, encoding="utf-8", newline="")
    code = main(["check", str(path)])
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "internal error" not in err
    return code, err


# ---------------------------------------------------------------- constants


def test_constant_squared_forty_times_is_refused_where_it_overflows():
    src = "const c0 = 3\n" + "".join(f"const c{i + 1} = c{i} * c{i}\n" for i in range(40)) + MACHINE
    text, d = refused(src)
    # 3^128 fits in 256 bits, 3^256 does not: the eighth squaring is the one refused.
    assert (d.pos.line, d.pos.column) == at(src, "c7 * c7")
    assert "2^256" in d.message and "hint:" in text


def test_literal_of_4301_digits_is_refused_at_the_literal(capsys, tmp_path):
    src = "const c = " + "9" * 4301 + "\n" + MACHINE
    code, err = check_cli(capsys, tmp_path, src)
    assert code == EXIT_INPUT
    assert "bad.esm:1:11: error: the number has 4301 digits" in err and "^" in err


def test_constant_product_past_the_limit_is_refused():
    src = "const a = " + "9" * 70 + "\nconst b = a * a * a\n" + MACHINE
    _, d = refused(src)
    assert (d.pos.line, d.pos.column) == (2, 11) and "2^256" in d.message


def test_folded_guard_constant_past_the_limit_is_refused():
    big = str(2**200)
    src = MACHINE.replace("S -> T", f"S -> T : [y < {big} * {big}]")
    _, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, big) and "2^256" in d.message


def test_constants_up_to_the_limit_are_exact():
    big = 2**limits.MAX_CONST_BITS
    src = f"const big = {big}\nconst half = big / 2 - big / 4 * 2\n" + MACHINE.replace(
        "S -> T", "S -> T : [y - big < half + 1]")
    r = esm.loads(src).check()
    assert r.states == 2


# ---------------------------------------------------------------- quantifiers, loops, machines


def test_three_nested_quantifiers_over_ten_thousand_are_refused_at_once():
    src = MACHINE + ("property p : always forall i in 0..9999 : forall j in 0..9999 :"
                     " forall k in 0..9999 : i + j + k >= y\n")
    text, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, "forall j")
    assert f"{limits.MAX_QUANTIFIED:,}" in d.message and "hint:" in text


def test_many_wide_quantifiers_side_by_side_are_refused():
    props = "".join(f"property p{n} : always forall i in 0..9999 : i >= y\n" for n in range(11))
    _, d = refused(MACHINE + props)
    assert d.pos.line == MACHINE.count("\n") + 11 and f"{limits.MAX_QUANTIFIED:,}" in d.message


def test_nested_quantifiers_within_the_limit_are_fine():
    src = MACHINE + "property p : always forall i in 0..99 : forall j in 0..99 : i * j >= y - 3\n"
    r = esm.loads(src).check()
    assert r.ok and all(p.holds for p in r.properties)


def test_nested_for_loops_with_an_empty_body_are_refused_at_once():
    src = MACHINE.replace("T -> S", "for i in 0..9999 {\n      for j in 0..9999 {\n      }\n    }\n    T -> S")
    _, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, "for j") and "100,000" in d.message


def test_ten_families_of_a_thousand_are_refused_at_the_one_past_the_limit():
    fams = "".join(f"esm F{n}[i : 0..999] {{\n  activity x : {{S, T}} = S\n}}\n" for n in range(10))
    src = fams + "system Sys = " + " || ".join(f"F{n}" for n in range(10)) + "\n"
    _, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, "esm F4")
    assert f"{limits.MAX_MACHINES:,} machines" in d.message


def test_a_machine_named_twice_in_a_system_is_still_an_error():
    src = "esm F[i : 0..2] {\n  activity x : {S} = S\n}\nsystem Sys = F || F[1]\n"
    _, d = refused(src)
    assert "appears twice" in d.message and (d.pos.line, d.pos.column) == at(src, "F[1]")


# ---------------------------------------------------------------- size of the text


def test_a_million_actions_are_refused_while_lexing(capsys, tmp_path):
    src = "esm A {\n  activity x : {S, T} = S\n  actions {\n" + "    S -> T\n" * 1_000_000 + "  }\n}\n"
    code, err = check_cli(capsys, tmp_path, src)
    assert code == EXIT_INPUT
    assert f"more than {limits.MAX_TOKENS:,} words, numbers and symbols" in err
    before = 15  # the tokens before the first action; each action is 3 (`S -> T`)
    line = 3 + -(-(limits.MAX_TOKENS + 1 - before) // 3)
    assert f"bad.esm:{line}:" in err


def test_comments_do_not_count_towards_the_size_limit():
    src = MACHINE + ("# " + "word " * 1000 + "\n") * 300
    assert esm.loads(src).check().states == 2


@pytest.mark.parametrize("op", ["->", "until"])
def test_a_chain_of_ten_thousand_is_refused_not_an_internal_error(capsys, tmp_path, op):
    src = MACHINE + "property p : always " + f" {op} ".join(["y"] * 10_000) + "\n"
    code, err = check_cli(capsys, tmp_path, src)
    assert code == EXIT_INPUT
    assert f"bad.esm:{MACHINE.count(chr(10)) + 1}:" in err and "nested more than 200 deep" in err


# ---------------------------------------------------------------- lines as the parser counts them


@pytest.mark.parametrize("layout", ["\f", "\v", "\u2028", "\u2029", "\x85", "\x1c"])
def test_layout_characters_in_a_comment_do_not_shift_the_caret(layout):
    src = f"# a comment {layout} with a break\n" + MACHINE.replace("T -> S", "T -> Q")
    text, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, "Q")
    assert "    T -> Q\n" in text.replace("\u2028", " ")


@pytest.mark.parametrize("layout", ["\f", "\v", "\u2028"])
def test_layout_characters_in_a_comment_keep_the_property_text(layout):
    src = f"# a comment {layout} with a break\n" + MACHINE + "property p : always y = 0\n"
    (prop,) = esm.loads(src).system().properties
    assert prop.text == "always y = 0"


def test_a_file_with_old_mac_line_endings_reads_as_lines():
    src = ("# the old Mac\n" + MACHINE + "property p : always y = 0\n").replace("\n", "\r")
    r = esm.loads(src).check()
    assert r.states == 2 and r.properties[0].holds


def test_positions_in_a_cr_only_file_count_lines(capsys, tmp_path):
    src = ("# the old Mac\n" + MACHINE.replace("T -> S", "T -> Q")).replace("\n", "\r")
    code, err = check_cli(capsys, tmp_path, src)
    line, column = at(src.replace("\r", "\n"), "Q")
    assert code == EXIT_INPUT and f"bad.esm:{line}:{column}: error:" in err
    assert "    T -> Q\n" in err


def test_crlf_files_keep_their_columns(capsys, tmp_path):
    src = MACHINE.replace("T -> S", "T -> Q").replace("\n", "\r\n")
    code, err = check_cli(capsys, tmp_path, src)
    line, column = at(MACHINE.replace("T -> S", "T -> Q"), "Q")
    assert code == EXIT_INPUT and f"bad.esm:{line}:{column}: error:" in err
    assert "\r" not in err


def test_warnings_of_a_cr_only_file_point_at_their_line(capsys, tmp_path):
    src = ("# the old Mac\n" + MACHINE.replace("T -> S", "T -> S : [y > 5]")).replace("\n", "\r")
    code, err = check_cli(capsys, tmp_path, src)
    line, column = at(src.replace("\r", "\n"), "T -> S")
    assert f"bad.esm:{line}:{column}: warning: action `T -> S : [y > 5]` can never be enabled" in err
    assert "    T -> S : [y > 5]\n" in err


# ---------------------------------------------------------------- random inputs

LAYOUT = "\f\v\r\x1c\x1d\x1e\x85\u2028\u2029 \t"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.text(alphabet=LAYOUT + "ab#/", max_size=12), min_size=1, max_size=4))
def test_comments_of_any_layout_keep_every_position(comments):
    header = "".join(f"# {c.replace(chr(13), ' ')}\n" for c in comments)
    src = header + MACHINE.replace("T -> S", "T -> Q")
    text, d = refused(src)
    assert (d.pos.line, d.pos.column) == at(src, "Q")
    assert "\n        T -> Q\n" in text


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-10**40, 10**40), min_size=1, max_size=9))
def test_constant_products_are_exact_or_refused_where_they_overflow(factors):
    src = "const c = " + " * ".join(f"({f})" for f in factors) + "\n" + MACHINE
    prefix, refused_at = 1, None
    for i, f in enumerate(factors):
        prefix *= f
        if abs(prefix) > limits.MAX_CONST:
            refused_at = i
            break
    if refused_at is None:
        resolver = Resolver(parse(src))
        resolver.resolve()
        assert resolver.consts["c"] == prefix
    else:
        _, d = refused(src)
        assert d.pos.line == 1 and "2^256" in d.message


def test_an_expression_whose_values_need_more_than_4096_bits_is_refused(capsys, tmp_path):
    product = "y"
    for _ in range(7):  # 128 factors of y: up to 8,064 bits
        product = f"({product} * {product})"
    src = MACHINE.replace("S -> T", f"S -> T : e[y : {product} % 4]").replace("  actions", "  events e\n  actions")
    code, err = check_cli(capsys, tmp_path, src)
    assert code == EXIT_INPUT and "may need 8,064 bits; at most 4,096" in err


def test_products_of_a_few_wide_variables_are_fine():
    src = MACHINE.replace("data y : 0..3 = 0", "data y : 0..4611686018427387904 = 2").replace(
        "S -> T", "S -> T : [y * y * y * y * y * y > 0]")
    assert esm.loads(src).check().states == 2


def test_a_machine_of_ten_thousand_variables_reads_each_in_its_slot():
    """Each use of a variable finds its slot in a map (a list search per use made this file take
    20 s); the guards and assignments still read and write the right variables."""
    src = dedent("""
        esm A {
          activity x : {S} = S
          data y[0..9999] : 0..1
          events e
          actions {
            for j in 0..9999 {
              S -> S : [y[j] = 0 and y[(j + 1) % 10000] = 0] e[y[j] : 1]
            }
          }
        }
    """)
    machine = esm.loads(src).system().machine("A")
    last = machine.actions[-1]
    assert last.guard_text == "y[9999] = 0 and y[0] = 0"
    assert [slot for slot, _ in last.assignments] == [10000]
