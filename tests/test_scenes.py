"""Scene files and `esm animate --scene`: the shipped scenes load, bind and run; the timed run ends
each actor's mode on its own event at the instant its local control says; bad scenes give
positioned errors (exit 2); a violated property turns frames red (exit 1); POV-Ray frames."""
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import esm
from esm.actors.damper import Damper
from esm.actors.pendulum import Pendulum
from esm.actors.kinds import KINDS
from esm.actors.scenefile import bind_scene, load_scene, parse_scene
from esm.actors.stage import plan_scene
from esm.base.errors import SpecError
from esm.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCENES = ["pendulum-clock", "damper-press", "tumbling-box", "biped-metronome"]


def system(name: str):
    return esm.load(ROOT / "specs" / f"{name}.esm").system()


def errors_of(text: str, bind: str | None = None) -> list:
    with pytest.raises(SpecError) as info:
        scene = parse_scene(text, "s.toml")
        if bind:
            bind_scene(scene, system(bind))
    return [d for d in info.value.diagnostics if d.severity == "error"]


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


@pytest.mark.parametrize("name", SCENES)
def test_shipped_scenes_load_bind_and_run_without_violations(name):
    play = plan_scene(system(name), load_scene(ROOT / "scenes" / f"{name}.toml"), 6.0, 10)
    assert play.stage.frames == 60 and not play.violations and not play.warnings
    assert play.events and not play.stage.violated.any()


def test_pendulum_clock_beats_at_each_half_period():
    scene = load_scene(ROOT / "scenes/pendulum-clock.toml")
    play = plan_scene(system("pendulum-clock"), scene, 10.0, 30)
    half = math.pi / math.sqrt(9.81 / 4.0)  # L = l + R = 4 m
    # β = 180°: the bob starts at its left extreme, so it reaches the right one half a period on.
    assert [(e.kind, round(e.time, 9)) for e in play.events] == [
        ("reach_right", round(half, 9)), ("reach_left", round(2 * half, 9)),
        ("reach_right", round(3 * half, 9)), ("reach_left", round(4 * half, 9))]
    # Every zero-time step is taken at once: the hands beat at each extreme.
    beats = [t for (step, _), t in zip(play.trace.steps, play.trace.times) if step.event == "tick"]
    assert np.allclose(beats, [half, 2 * half, 3 * half, 4 * half])
    bob = next(p for p in play.stage.parts if p.name == "pendulum_bob")
    assert bob.points[0, 0, 0] == pytest.approx(-4 * math.sin(math.radians(20)))


def test_damper_bottoms_when_the_closed_form_reaches_the_position():
    play = plan_scene(system("damper-press"), load_scene(ROOT / "scenes/damper-press.toml"), 10.0, 30)
    first = play.events[0]
    assert first.kind == "bottom"
    exact = Damper(1.0, 40.0, 4.0)
    crossing = brentq(lambda t: exact.step_response(20.0, t) - 0.4, 0.01, 0.5)
    assert first.time == pytest.approx(crossing, abs=2e-3)  # 3.6 at 1 ms is first order
    kinds = [e.kind for e in play.events]
    assert kinds[:4] == ["bottom", "settle", "bottom", "settle"]
    rod = next(p for p in play.stage.parts if p.name == "damper_rod")
    top = rod.points[:, 1, 1]
    assert top[0] == pytest.approx(1.6, abs=1e-9) and top.min() <= 1.6 - 0.4 + 1e-3
    assert top.max() > 1.6  # released, it overshoots its rest (ζ = 0.32)


def test_the_box_spun_about_its_intermediate_axis_flips_over():
    play = plan_scene(system("tumbling-box"), load_scene(ROOT / "scenes/tumbling-box.toml"), 10.0, 10)
    assert [(e.kind, e.time) for e in play.events] == [("spun", 1.0)]
    (box,) = play.stage.parts
    y_axis = box.points[:, 2, :] / 0.3  # the body's y half-axis, in world axes
    assert np.allclose(np.linalg.norm(y_axis, axis=1), 1.0)
    # Spun about y, it keeps y for a while, then the intermediate-axis instability turns it over.
    assert y_axis[10, 1] > 0.9 and y_axis[:, 1].min() < -0.9


def test_a_scene_with_legs_walks_them_to_the_actors_beat():
    scene = load_scene(ROOT / "scenes/biped-metronome.toml")
    assert scene.gait is not None and len(scene.gait.legs) == 2
    play = plan_scene(system("biped-metronome"), scene, 4.0, 30)
    lifts = [round(e.time, 9) for e in play.events if e.kind == "lift"]
    beats = [round(e.time, 9) for e in play.events if e.kind.startswith("reach")]
    half = math.pi * math.sqrt(0.2485 / 9.81)  # 0.50001 s: each lift waits for its beat
    assert np.allclose(beats, half * np.arange(1, 8))
    assert np.allclose(lifts, half * np.arange(8))  # Girard's instants (every 0.5 s), on the beat
    names = [p.name for p in play.stage.parts]
    assert names[:3] == ["leg_0", "leg_1", "body"] and "metronome_bob" in names
    # The legs are the walk's: the foot of a planted leg does not slide.
    foot = play.stage.parts[1].points[:, -1, :]
    assert np.ptp(foot[14:29, 0]) < 1e-6  # the right foot is down from 0.4 s to 1.0 s


def test_a_scene_names_a_gait_file_that_exists():
    errors = errors_of('gait = "nowhere.toml"\n' + PENDULUM)
    assert errors[0].pos.line == 1 and "no gait file `nowhere.toml`" in errors[0].message


def test_every_kind_is_documented_and_declares_its_keys():
    doc = (ROOT / "docs/scenes.md").read_text()
    for name, kind in KINDS.items():
        assert f'`kind = "{name}"`' in doc, name
        for key in kind.params:
            assert f"`{key}`" in doc, (name, key)


PENDULUM = """\
name = "p"
[actors.bob]
kind = "pendulum"
machine = "PENDULUM"
amplitude = 20
phase = 180
[actors.bob.modes.ToRight]
until = "right"
event = "reach_right"
"""


@pytest.mark.parametrize("old, new, fragment, message", [
    ('kind = "pendulum"', 'kind = "pendulm"', "kind =", "no kind `pendulm`"),
    ('amplitude = 20', 'amplitude = 200', "amplitude", "outside [0, 90]"),
    ('amplitude = 20', 'amplitud = 20', "amplitud", "unknown key `amplitud`"),
    ('until = "right"', 'until = "rigth"', "until", "cannot end `until = \"rigth\"`"),
    ('until = "right"\n', '', "event =", "has `event` but no `until`"),
    ('machine = "PENDULUM"\n', '', "[actors.bob]", "missing `machine`"),
    ('phase = 180', 'phase = "half"', "phase", "must be a number"),
    ('name = "p"', 'name = "p"\nlength = = 3', "length", "not valid TOML"),
])
def test_bad_scene_files_are_positioned(old, new, fragment, message):
    hit = positioned_error(PENDULUM.replace(old, new), message, fragment)
    if "pendulm" in new:
        assert "pendulum" in (hit.hint or "")


@pytest.mark.parametrize("old, new, fragment, message", [
    ('machine = "PENDULUM"', 'machine = "PENDULM"', "machine", "has no machine `PENDULM`"),
    ("modes.ToRight]", "modes.ToRite]", "modes.ToRite", "has no activity `ToRite`"),
    ('event = "reach_right"', 'event = "reach_left"', "event", "labels no action of `PENDULUM` leaving `ToRight`"),
    ('event = "reach_right"', 'event = "bang"', "event", "is not an event"),
])
def test_bindings_are_checked_against_the_spec(old, new, fragment, message):
    positioned_error(PENDULUM.replace(old, new), message, fragment, bind="pendulum-clock")


def positioned_error(text: str, message: str, fragment: str, bind: str | None = None):
    """The error of `text` saying `message`, asserted to be at the line of `fragment`."""
    errors = errors_of(text, bind=bind)
    assert any(message in e.message for e in errors), [e.message for e in errors]
    hit = next(e for e in errors if message in e.message)
    assert hit.pos.line == line_of(text, fragment)
    return hit


def test_a_step_too_coarse_for_the_damper_is_an_error_at_the_step():
    text = (ROOT / "scenes/damper-press.toml").read_text().replace("length = 1.0", "length = 1.0\nstep = 0.02")
    errors = errors_of(text)
    assert len(errors) == 1 and errors[0].pos.line == line_of(text, "step = 0.02")
    assert "too coarse" in errors[0].message and "use step = 0.0025 or less" in errors[0].hint


def test_a_step_too_coarse_for_the_rotation_is_an_error_at_the_step(tmp_path):
    text = """\
[actors.box]
kind = "rotating-body"
machine = "DAMPER"
angular_velocity = [0.5, 8.0, 0.2]
step = 0.2
"""
    with pytest.raises(SpecError) as info:
        plan_scene(system("damper-press"), parse_scene(text, "r.toml"), 2.0, 10)
    (error,) = info.value.diagnostics
    assert error.pos.line == 5 and "too coarse" in error.message and "use step =" in error.hint


def test_a_violated_property_turns_frames_red_and_exits_1(tmp_path, capsys):
    spec = tmp_path / "bad.esm"
    spec.write_text((ROOT / "specs/damper-press.esm").read_text()
                    + "property never_released : never DAMPER@Released\n")
    out = tmp_path / "d.gif"
    # `esm check` finds the violation; the animation shows when it happens.
    code = main(["animate", str(spec), "--scene", str(ROOT / "scenes/damper-press.toml"), "-o", str(out),
                 "--duration", "1", "--fps", "10", "--size", "160x120"])
    assert code == 1
    err = capsys.readouterr().err
    assert "violates property `never_released`" in err
    play = plan_scene(esm.load(spec).system(), load_scene(ROOT / "scenes/damper-press.toml"), 1.0, 10)
    assert not play.stage.violated[:2].any() and play.stage.violated[3:].all()
    import imageio.v3 as iio

    frames = list(iio.imread(out, index=None))
    assert len(frames) == 10
    assert tuple(frames[9][2, 2, :3]) != tuple(frames[0][2, 2, :3])  # red sky once violated


def test_animate_scene_gif_and_trace_out(tmp_path, capsys):
    out, run = tmp_path / "clock.mp4", tmp_path / "run.json"
    assert main(["animate", str(ROOT / "specs/pendulum-clock.esm"), "--scene",
                 str(ROOT / "scenes/pendulum-clock.toml"), "-o", str(out), "--duration", "5",
                 "--fps", "6", "--size", "160x120", "--trace-out", str(run)]) == 0
    assert out.stat().st_size > 1000
    assert "30 frames at 6 fps" in capsys.readouterr().err
    from esm.check.trace import load_trace

    trace = load_trace(str(run), system("pendulum-clock"))
    # Replaying the run's trace keeps its instants.
    again = plan_scene(system("pendulum-clock"), load_scene(ROOT / "scenes/pendulum-clock.toml"), 5.0, 6, trace)
    assert np.allclose(again.trace.times, trace.times)


def test_an_untimed_trace_gets_the_actors_instants():
    spec = esm.load(ROOT / "specs/damper-press.esm")
    live = plan_scene(spec.system(), load_scene(ROOT / "scenes/damper-press.toml"), 4.0, 10)
    from esm.check.trace import Trace

    untimed = Trace(live.trace.system, live.trace.initial, list(live.trace.steps))
    replay = plan_scene(spec.system(), load_scene(ROOT / "scenes/damper-press.toml"), 4.0, 10, untimed)
    assert np.allclose(replay.trace.times, live.trace.times)


def test_scene_and_gait_options_that_do_not_mix(capsys):
    base = ["animate", str(ROOT / "specs/biped.esm"), "-o", "/tmp/never.gif", "--gait", str(ROOT / "gaits/biped.toml")]
    assert main(base + ["--pov-dir", "/tmp/never"]) == 2
    assert "give it with --renderer povray" in capsys.readouterr().err
    if shutil.which("povray"):
        assert main(base + ["--renderer", "povray", "--strip"]) == 2
        assert "with --renderer povray write it apart with --footfall" in capsys.readouterr().err
    assert main(["animate", str(ROOT / "specs/damper-press.esm"), "-o", "/tmp/never.gif", "--scene",
                 str(ROOT / "scenes/damper-press.toml"), "--strip"]) == 2
    assert "a scene (--scene) has none" in capsys.readouterr().err


def test_povray_missing_is_exit_2_naming_the_package(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    code = main(["animate", str(ROOT / "specs/damper-press.esm"), "--scene",
                 str(ROOT / "scenes/damper-press.toml"), "-o", str(tmp_path / "d.gif"), "--renderer", "povray"])
    assert code == 2
    err = capsys.readouterr().err
    assert "`povray`" in err and "Debian's package `povray`" in err
    assert not (tmp_path / "d.gif").exists()


@pytest.mark.skipif(shutil.which("povray") is None, reason="POV-Ray (Debian's povray) not installed")
def test_povray_renders_tiny_frames_and_keeps_the_seeds_files(tmp_path):
    from esm.drawing.povray import PovrayRenderer

    play = plan_scene(system("pendulum-clock"), load_scene(ROOT / "scenes/pendulum-clock.toml"), 0.2, 10)
    with PovrayRenderer(play.stage, (64, 48), keep=tmp_path / "pov", antialias=None, quality=4) as r:
        first, second = r.render(0).copy(), r.render(1).copy()
    assert first.shape == (48, 64, 4) and second.shape == (48, 64, 4)
    files = sorted(p.name for p in (tmp_path / "pov").iterdir())
    assert "scene.pov" in files and "frame00000.inc" in files and "frame00001.inc" in files
    inc = (tmp_path / "pov" / "frame00000.inc").read_text()
    assert "#declare P_pendulum_bob = array[1]" in inc
    assert not np.array_equal(first, second)  # the bob moved
    assert first[..., :3].std() > 10  # a shaded picture, not a blank one


@pytest.mark.skipif(shutil.which("povray") is None, reason="POV-Ray (Debian's povray) not installed")
def test_povray_draws_a_walk_in_3d(tmp_path, capsys):
    out = tmp_path / "hex.gif"
    assert main(["animate", str(ROOT / "specs/hexapod-tripod.esm"), "--gait", str(ROOT / "gaits/hexapod-tripod.toml"),
                 "-o", str(out), "--renderer", "povray", "--duration", "0.2", "--fps", "10", "--size", "64x64",
                 "--pov-dir", str(tmp_path / "pov"), "-q"]) == 0
    inc = (tmp_path / "pov" / "frame00001.inc").read_text()
    assert inc.count("#declare P_leg_") == 6 and "#declare CameraX" in inc and "#declare P_body" in inc
    import imageio.v3 as iio

    assert len(list(iio.imread(out, index=None))) == 2


@settings(max_examples=40, deadline=None)
@given(amplitude=st.floats(1, 60), phase=st.floats(-180, 180), length=st.floats(0.2, 3.0))
def test_the_pendulums_events_fall_at_its_closed_forms_instants(amplitude, phase, length):
    text = PENDULUM.replace("amplitude = 20", f"amplitude = {amplitude!r}").replace(
        "phase = 180", f"phase = {phase!r}") + '[actors.bob.modes.ToLeft]\nuntil = "left"\nevent = "reach_left"\n'
    text = text.replace('machine = "PENDULUM"', f'machine = "PENDULUM"\nlength = {length!r}\npivot = [0, 5, 0]')
    play = plan_scene(system("pendulum-clock"), parse_scene(text), 12.0, 5)
    model = Pendulum(length, 1.0, 9.81, math.radians(amplitude), math.radians(phase), (0.0, 5.0, 0.0))
    now, expected = 0.0, []
    for where in ["right", "left"] * 20:
        now = model.next_time(now, where)
        if now > 12.0 + 1e-9:
            break
        expected.append(now)
    assert np.allclose([e.time for e in play.events], expected)
    assert [e.kind for e in play.events] == ["reach_right", "reach_left"] * (len(expected) // 2) + \
        ["reach_right"] * (len(expected) % 2)


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_mangled_scene_files_never_crash(data):
    text = (ROOT / "scenes/damper-press.toml").read_text()
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(text)))
        cut = data.draw(st.integers(0, 6))
        junk = data.draw(st.sampled_from(["", "[", "]", "=", '"', "0", "-1e9", "x", "\n", "{", "1e999",
                                          "modes", "until", "reach", "kind", "actors."]))
        text = text[:at] + junk + text[at + cut:]
    try:
        scene = parse_scene(text, "m.toml")
    except SpecError as exc:
        assert all(d.message for d in exc.diagnostics)
        return
    try:
        plan_scene(system("damper-press"), scene, 1.0, 5)
    except SpecError:
        pass


def test_the_stick_renderer_draws_each_ball_where_its_actor_is():
    """The pendulum clock's bob (a ball part) is drawn at its projected centre, frame by frame:
    the pixel there is not the sky, and a pixel well away from every part is."""
    from esm.drawing.stage import StageRenderer

    play = plan_scene(system("pendulum-clock"), load_scene(ROOT / "scenes/pendulum-clock.toml"), 2.0, 5)
    renderer = StageRenderer(play.stage, (320, 240))
    balls = [p for p in play.stage.parts if p.shape == "ball"]
    assert balls
    for i in (0, 4, 9):
        frame = renderer.render(i).copy()
        for ball in balls:
            row, col = renderer.to_pixel(ball.points[i, 0])
            assert tuple(frame[row, col, :3]) != (255, 255, 255), (ball.name, i)
        assert tuple(frame[3, 3, :3]) == (255, 255, 255)  # the sky in the top-left corner
