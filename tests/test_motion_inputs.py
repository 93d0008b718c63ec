"""Bad motion inputs are exit 2 with a positioned message, never exit 70: gait numbers out of their
documented ranges, TOML too deep or with huge integers, frame counts of zero or a billion, a gait
whose lift/touchdown or support/transfer are swapped. And the animation's view holds the figure."""
from pathlib import Path

import numpy as np
import pytest
from test_gaitfile import errors_of as gait_errors
from test_gaitfile import line_of
from test_render import girard_walk  # noqa: F401 (a fixture)

import esm
from esm.base.errors import InputError, SpecError
from esm.cli import main
from esm.motion.gaitfile import bind_gait, load_gait, parse_gait
from esm.motion.walk import frame_count, plan_walk

ROOT = Path(__file__).resolve().parent.parent
BIPED_SPEC = str(ROOT / "specs/biped.esm")
BIPED_GAIT = ROOT / "gaits/biped.toml"
BIPED = BIPED_GAIT.read_text()


def animate(tmp_path, gait_text: str | None = None, *args: str, spec: str = BIPED_SPEC) -> int:
    gait = BIPED_GAIT
    if gait_text is not None:
        gait = tmp_path / "g.toml"
        gait.write_text(gait_text)
    return main(["animate", spec, "--gait", str(gait), "-o", str(tmp_path / "w.gif"), "-q", *args])


# ---------------------------------------------------------------- gait numbers

@pytest.mark.parametrize("old, new, key, message", [
    ("period = 1.0", "period = 1e300", "period", "`period` = 1e+300 is outside [0.01, 3600]"),
    ("period = 1.0", "period = 0.0", "period", "`period` = 0 is outside [0.01, 3600]"),
    ("velocity = 0.5", "velocity = 1e200", "velocity", "`velocity` = 1e+200 is outside (0, 100]"),
    ("step_height = 0.07", "step_height = -1", "step_height", "`step_height` = -1 is outside (0, 100]"),
    ("height = 0.76", "height = 1e308", "height", "`height` = 1e+308 is outside (0, 100]"),
    ("{ a = 0.42 }", "{ a = 1e308 }", "chain", "`a` = 1e+308 is outside [0, 100]"),
    ("{ a = 0.42 }", "{ a = 0.42, alpha = 1e9 }", "chain", "`alpha` = 1e+09 is outside [-360, 360]"),
    ("rest = [10, -25]", "rest = [10, 1e300]", "rest", "`rest` must be a list of 2 numbers in [-360, 360]"),
    ("hip = [0.0, 0.0, 0.09]", "hip = [0.0, 0.0, 1e300]", "hip", "`hip` must be a list of 3 numbers in [-100, 100]"),
    ("period = 1.0", "period = " + "9" * 400, "period", "`period` = 999999"),
    ("phase = 0.5", "phase = " + "9" * 400, "phase", "`phase` = 999999"),
    ("hip = [0.0, 0.0, 0.09]", "hip = [0.0, 0.0, " + "9" * 400 + "]", "hip", "`hip` must be a list"),
])
def test_gait_numbers_outside_their_range_are_positioned_errors(old, new, key, message):
    text = BIPED.replace(old, new, 1)
    assert text != BIPED
    errs = gait_errors(text)
    assert message in errs[0].message
    assert errs[0].pos.line == line_of(text, new)


@pytest.mark.parametrize("value", ["1e300", "9" * 400, "inf", "nan"])
def test_animate_refuses_huge_gait_values_with_exit_2(tmp_path, capsys, value):
    assert animate(tmp_path, BIPED.replace("period = 1.0", f"period = {value}")) == 2
    err = capsys.readouterr().err
    assert f"g.toml:{line_of(BIPED, 'period')}:1: error: `period`" in err and "internal error" not in err


@pytest.mark.parametrize("nested", ["[" * 500 + "]" * 500, "{ a = " * 500 + "1" + " }" * 500])
def test_deeply_nested_toml_is_a_positioned_error(nested):
    text = "name = 'deep'\nx = " + nested + "\n" + BIPED
    (err,) = gait_errors(text)
    assert "nested" in err.message and err.pos.line == 2 and err.pos.column > 4


def test_nesting_inside_strings_and_comments_does_not_count():
    text = BIPED.replace('name = "biped walk"', 'name = "' + "[" * 300 + '"  # ' + "{" * 300)
    assert parse_gait(text).name.startswith("[[[")


@pytest.mark.parametrize("digits", [400, 5000])
def test_an_integer_of_thousands_of_digits_is_a_positioned_error(digits):
    text = BIPED + "\nwhatever = " + "7" * digits + "\n"
    errs = gait_errors(text)
    assert errs[0].pos.line == line_of(text, "whatever")
    if digits > 4300:  # more than Python converts: tomllib's ValueError has no position
        assert "too long" in errs[0].message and errs[0].pos.column == 12


def test_a_deep_dotted_key_is_shown_briefly():
    text = BIPED.replace("period = 1.0", "period" + ".a" * 3000 + " = 1")
    errs = gait_errors(text)
    assert any("`period` must be a number" in e.message and len(e.message) < 200 for e in errs)


# ---------------------------------------------------------------- frame counts

@pytest.mark.parametrize("duration, fps, message", [
    (0.001, 30, "no frame"),
    (1.0, 1e9, "1e+09 frames"),
    (1e300, 30, "frames"),
    (1e300, 1e300, "frames"),
])
def test_frame_count_is_at_least_one_and_capped(duration, fps, message):
    with pytest.raises(InputError) as info:
        frame_count(duration, fps)
    assert message in str(info.value)


def test_frame_count_in_range():
    assert frame_count(1.5, 8) == 12 and frame_count(0.02, 30) == 1


@pytest.mark.parametrize("args, message", [
    (["--duration", "0.001"], "no frame"),
    (["--fps", "1e9"], "3e+09 frames"),
    (["--duration", "1e300"], "at most 100000"),
])
def test_animate_refuses_zero_or_a_billion_frames_with_exit_2(tmp_path, capsys, args, message):
    assert animate(tmp_path, None, *args) == 2
    err = capsys.readouterr().err
    assert message in err and "internal error" not in err and "--duration" in err


def test_a_long_period_default_duration_is_refused_before_the_run(tmp_path, capsys):
    text = BIPED.replace("period = 1.0", "period = 3600").replace("velocity = 0.5", "velocity = 0.001")
    assert animate(tmp_path, text) == 2
    assert "three periods" in capsys.readouterr().err


# ---------------------------------------------------------------- swapped bindings

BIPED_SYSTEM = None


def bind_errors(text: str) -> list:
    global BIPED_SYSTEM
    BIPED_SYSTEM = BIPED_SYSTEM or esm.load(BIPED_SPEC).system()
    gait = parse_gait(text, "g.toml")
    with pytest.raises(SpecError) as info:
        bind_gait(gait, BIPED_SYSTEM)
    return [d for d in info.value.diagnostics if d.severity == "error"]


def swap(text: str, a: str, b: str) -> str:
    return text.replace(a, "\0").replace(b, a).replace("\0", b)


def test_swapped_lift_and_touchdown_is_an_error_at_lift():
    text = swap(BIPED, '"alpha_E"', '"beta_E"')
    errs = bind_errors(text)
    assert len(errs) == 1
    (err,) = errs
    assert "leg `left`" in err.message and "`beta_E`" in err.message and "T_E -> S_E" in err.message
    assert err.pos.line == line_of(text, 'lift = "beta_E"')
    assert "swap" in err.hint and "lift" in err.hint and "touchdown" in err.hint


def test_swapped_support_and_transfer_is_an_error():
    text = swap(BIPED, '"S_D"', '"T_D"')
    (err,) = bind_errors(text)
    assert "leg `right`" in err.message and "S_D -> T_D" in err.message
    assert "support" in err.hint and "transfer" in err.hint


def test_a_lift_event_on_a_self_loop_names_the_right_event():
    spec = esm.loads("""
esm P {
  activity x : {S, T} = S
  events a, b, c
  actions {
    S -> T : a
    T -> S : b
    S -> S : c
  }
}
system Sys = P
""")
    gait = parse_gait(BIPED.replace("P_E", "P").replace("S_E", "S").replace("T_E", "T")
                      .replace("alpha_E", "c").replace("beta_E", "b")
                      .split("[legs.right]")[0], "g.toml")
    with pytest.raises(SpecError) as info:
        bind_gait(gait, spec.system())
    (err,) = info.value.diagnostics
    assert "labels no action from S to T" in err.message and "`a`" in err.hint


def test_swapped_binding_exits_2(tmp_path, capsys):
    text = swap(BIPED, '"alpha_D"', '"beta_D"')
    assert animate(tmp_path, text) == 2
    line = line_of(text, 'lift = "beta_D"')
    assert f"g.toml:{line}:" in capsys.readouterr().err


# ---------------------------------------------------------------- the view holds the figure

@pytest.fixture(scope="module")
def quadruped_scene():
    system = esm.load(ROOT / "specs/quadruped-wave.esm").system()
    return plan_walk(system, load_gait(ROOT / "gaits/quadruped-wave.toml"), 2.4, 10).scene


def drawn_points(renderer, i: int) -> np.ndarray:
    scene = renderer.scene
    camera = float(np.mean(scene.body[i, :, 0]))
    points = np.concatenate([scene.body[i]] + [leg[i] for leg in scene.legs])
    return renderer._tip(i, points) - [camera, 0.0]


@pytest.mark.parametrize("size", [(640, 480), (160, 480), (640, 120), (64, 64)])
def test_every_leg_of_every_frame_fits_in_the_frame(quadruped_scene, size):
    from esm.drawing.render import FrameRenderer

    renderer = FrameRenderer(quadruped_scene, size)
    (left, right), (bottom, top) = renderer.ax.get_xlim(), renderer.ax.get_ylim()
    for i in range(quadruped_scene.frames):
        pts = drawn_points(renderer, i)
        assert pts[:, 0].min() > left and pts[:, 0].max() < right, i
        assert pts[:, 1].min() > bottom and pts[:, 1].max() < top, i


def test_the_fallen_figure_stays_in_the_frame(girard_walk):
    from esm.drawing.render import FrameRenderer

    scene = girard_walk.scene
    assert scene.violated.any()
    renderer = FrameRenderer(scene, (640, 480))
    (left, right), (bottom, top) = renderer.ax.get_xlim(), renderer.ax.get_ylim()
    for i in range(scene.frames):
        pts = drawn_points(renderer, i)
        assert left < pts[:, 0].min() and pts[:, 0].max() < right, i
        assert bottom < pts[:, 1].min() and pts[:, 1].max() < top, i


def test_support_feet_stand_on_the_ground(quadruped_scene):
    from esm.drawing.render import FrameRenderer

    renderer = FrameRenderer(quadruped_scene, (640, 480))
    near, far = renderer.ground_lines
    ky = quadruped_scene.depth[1]
    for k, leg in enumerate(quadruped_scene.legs):
        support = ~quadruped_scene.airborne[k]
        feet_y = leg[support, -1, 1]
        # On the ground plane (y = 0 before the oblique shift), between the strip's two edges,
        # and on the drawn edge for the outermost legs.
        assert np.all(feet_y <= far + 1e-9) and np.all(feet_y >= near - 1e-9)
        assert np.allclose(np.minimum(abs(feet_y - near), abs(feet_y - far)), 0.0, atol=1e-6)
    assert near == pytest.approx(ky * 0.1) and far == pytest.approx(-ky * 0.1)


def test_an_unreachable_foot_in_a_long_fast_walk_is_refused_at_once():
    # 3 periods of 360 s at 5 fps are 5,400 frames, every one out of reach: the IK stops at the
    # first (it used to solve them all, half a minute, before refusing the walk).
    text = (BIPED.replace("period = 1.0", "period = 360").replace("velocity = 0.5", "velocity = 99.9")
            .replace("height = 0.76", "height = 0.01"))
    with pytest.raises(SpecError, match="out of reach"):
        plan_walk(esm.load(BIPED_SPEC).system(), parse_gait(text, "g.toml"), None, 5)


def test_a_quoted_table_name_holding_a_dot_is_found_again():
    # `[actors."x.y"]` is the table ("actors", "x.y"): its keys' errors point at their lines.
    from esm.motion.tomlfile import locate

    source = 'name = "t"\n\n[actors."x.y"]\nkind = "pendulum"\nlength = -1.0\n'
    assert locate(source, ("actors", "x.y"), "length").line == 5
    assert locate(source, ("actors", "x.y"), None).line == 3
