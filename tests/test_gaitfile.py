"""Gait files: the shipped gaits load and bind; Girard's equations; bad files give positioned errors."""
from pathlib import Path

import pytest

import esm
from esm.base.errors import SpecError
from esm.motion.gaitfile import bind_gait, load_gait, parse_gait

ROOT = Path(__file__).resolve().parent.parent
PAIRS = [("biped", "biped"), ("quadruped-wave", "quadruped-wave"), ("hexapod-tripod", "hexapod-tripod"),
         ("hexapod-tripod-sync", "hexapod-tripod-sync"), ("quadruped-trot", "quadruped-trot")]

GOOD = """\
period = 1.0
velocity = 0.5
stride = 0.3
step_height = 0.05

[body]
height = 0.7

[defaults]
chain = [ { a = 0.4 }, { a = 0.4 } ]

[legs.left]
machine = "P_E"
support = "S_E"
transfer = "T_E"
lift = "alpha_E"
touchdown = "beta_E"
phase = 0.5
hip = [0.0, 0.0, 0.1]

[legs.right]
machine = "P_D"
support = "S_D"
transfer = "T_D"
lift = "alpha_D"
touchdown = "beta_D"
phase = 0.0
hip = [0.0, 0.0, -0.1]
"""


def errors_of(text: str) -> list:
    with pytest.raises(SpecError) as info:
        parse_gait(text, "g.toml")
    return [d for d in info.value.diagnostics if d.severity == "error"]


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


@pytest.mark.parametrize("spec, gait", PAIRS)
def test_shipped_gaits_load_and_bind(spec, gait):
    g = load_gait(ROOT / "gaits" / f"{gait}.toml")
    bind_gait(g, esm.load(ROOT / "specs" / f"{spec}.esm").system())
    assert g.legs and all(len(leg.rest) == len(leg.links) for leg in g.legs)


def test_girards_equations():
    g = parse_gait(GOOD)
    assert g.support_time == pytest.approx(0.3 / 0.5)  # 8.1
    assert g.support_phase == pytest.approx(0.6)  # 8.2
    assert g.transfer_time == pytest.approx(1.0 - 0.6)  # 8.3
    assert [leg.name for leg in g.legs] == ["left", "right"]
    assert g.leg("left").links == g.leg("right").links  # from [defaults]


def test_toml_syntax_error_has_line_and_column():
    text = GOOD.replace("stride = 0.3", "stride = = 0.3")
    (err,) = errors_of(text)
    assert err.pos.line == line_of(text, "stride") and err.pos.column > 1
    assert "not valid TOML" in err.message


def test_support_time_longer_than_the_period():
    text = GOOD.replace("stride = 0.3", "stride = 0.6")
    (err,) = errors_of(text)
    assert "support time" in err.message and "1.2" in err.message
    assert err.pos.line == line_of(text, "stride")
    assert "stride" in err.hint


def test_missing_field_names_the_leg_table():
    text = GOOD.replace('lift = "alpha_D"\n', "")
    (err,) = errors_of(text)
    assert "missing `lift`" in err.message and "legs.right" in err.message
    assert err.pos.line == line_of(text, "[legs.right]")


def test_missing_top_level_field():
    (err,) = errors_of(GOOD.replace("velocity = 0.5\n", ""))
    assert "missing `velocity`" in err.message


def test_unknown_key_suggests_the_right_one():
    text = GOOD.replace("step_height", "step_hieght")
    errs = errors_of(text)
    unknown = [e for e in errs if "unknown key" in e.message]
    assert unknown and unknown[0].hint == "did you mean `step_height`?"
    assert unknown[0].pos.line == line_of(text, "step_hieght")


def test_wrong_types_and_ranges():
    text = GOOD.replace("phase = 0.5", 'phase = 1.5').replace("hip = [0.0, 0.0, 0.1]", "hip = [0.0, 0.1]")
    messages = [e.message for e in errors_of(text)]
    assert any("`phase` = 1.5 is outside [0, 1)" in m for m in messages)
    assert any("`hip` must be a list of 3 numbers" in m for m in messages)


def test_foot_out_of_reach_names_the_leg():
    text = GOOD.replace("height = 0.7", "height = 0.9")
    errs = errors_of(text)
    assert any("leg `left`" in e.message and "out of reach" in e.message for e in errs)
    # The chain comes from [defaults], so that is where the error points.
    assert errs[0].pos.line == line_of(text, "chain =")


def test_two_legs_on_one_machine():
    text = GOOD.replace('machine = "P_D"', 'machine = "P_E"')
    assert any("both bound to machine `P_E`" in e.message for e in errors_of(text))


def test_bound_names_are_checked_against_the_system():
    system = esm.load(ROOT / "specs" / "biped.esm").system()
    text = (GOOD.replace('machine = "P_D"', 'machine = "P_DD"')
            .replace('transfer = "T_E"', 'transfer = "T_X"')
            .replace('touchdown = "beta_E"', 'touchdown = "gamma_E"'))
    gait = parse_gait(text, "g.toml")
    with pytest.raises(SpecError) as info:
        bind_gait(gait, system)
    errs = {d.message: d for d in info.value.diagnostics}
    machine = next(d for m, d in errs.items() if "no machine `P_DD`" in m)
    assert machine.hint == "did you mean `P_D`?" and machine.pos.line == line_of(text, '"P_DD"')
    activity = next(d for m, d in errs.items() if "no activity `T_X`" in m)
    assert activity.pos.line == line_of(text, '"T_X"')
    event = next(d for m, d in errs.items() if "no event `gamma_E`" in m)
    assert event.pos.line == line_of(text, '"gamma_E"')


def test_rendered_error_shows_file_line_and_caret():
    text = GOOD.replace("stride = 0.3", "stride = 0.6")
    with pytest.raises(SpecError) as info:
        parse_gait(text, "gaits/g.toml")
    rendered = info.value.render()
    assert rendered.startswith(f"gaits/g.toml:{line_of(text, 'stride')}:1: error:")
    assert "^" in rendered and "hint:" in rendered


def test_top_level_keys_under_a_table_header_get_a_hint_to_remove_it(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text("[gait]\nperiod = 1.0\nvelocity = 0.5\nstride = 0.8\n")
    with pytest.raises(SpecError) as info:
        load_gait(path)
    first = info.value.diagnostics[0]
    assert first.message == "unknown key `gait` in the gait file"
    assert first.hint == "`period, stride, velocity` belong directly in the gait file: remove the `[gait]` header"
