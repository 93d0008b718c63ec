"""Scene parameters inside their documented ranges never crash nor run out of memory: the work of
each integrating kind is bounded before its arrays are allocated, and a scene over the bound is
an error at its key with a value that fits (docs/scenes.md)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import esm
from esm.actors.kinds import KINDS, MAX_DAMPER_SAMPLES
from esm.actors.scenefile import parse_scene
from esm.actors.stage import plan_scene
from esm.base.errors import SpecError

ROOT = Path(__file__).resolve().parent.parent
HEAVY = bool(os.environ.get("ESM_HEAVY"))
DAMPER = (ROOT / "scenes/damper-press.toml").read_text()
BOX = (ROOT / "scenes/tumbling-box.toml").read_text()
PATH = (ROOT / "scenes/biped-path.toml").read_text()


def system(name: str):
    return esm.load(ROOT / "specs" / f"{name}.esm").system()


def the_error(text: str, filename: str = "s.toml", duration: float | None = None, spec: str | None = None):
    """The one error of a scene text (reading it, or running it against `spec`)."""
    with pytest.raises(SpecError) as info:
        scene = parse_scene(text, filename)
        if spec is not None:
            plan_scene(system(spec), scene, duration, 5)
    errors = [d for d in info.value.diagnostics if d.severity == "error"]
    assert len(errors) == 1, [e.message for e in errors]
    return errors[0]


def at_line_of(error, text: str, fragment: str) -> None:
    assert error.pos.line == next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line), \
        (error.pos, error.message)


def hinted(error, pattern: str) -> float:
    found = re.search(pattern, error.hint)
    assert found, error.hint
    return float(found[1])


@pytest.mark.parametrize("mass", ["1e-300", "1e-100", "1e-12"])
def test_a_light_damper_is_an_error_at_its_mass_with_a_mass_that_fits(mass):
    text = DAMPER.replace("mass = 1.0 ", f"mass = {mass} ")
    error = the_error(text)
    at_line_of(error, text, f"mass = {mass}")
    assert "steps of eq. 3.6" in error.message and f"more than the {MAX_DAMPER_SAMPLES:,}" in error.message
    enough = hinted(error, r"a mass of at least (\S+) kg")
    parse_scene(DAMPER.replace("mass = 1.0 ", f"mass = {enough!r} "))  # fits
    stiffest = hinted(error, r"a stiffness of at most (\S+) N/m")
    parse_scene(DAMPER.replace("mass = 1.0 ", f"mass = {mass} ").replace("stiffness = 40.0", f"stiffness = {stiffest!r}"))


def test_a_damper_step_too_fine_is_an_error_at_the_step_with_one_that_fits():
    text = DAMPER.replace("length = 1.0", "length = 1.0\nstep = 1e-9")
    error = the_error(text)
    at_line_of(error, text, "step = 1e-9")
    coarse = hinted(error, r"use step = (\S+) or more")
    parse_scene(DAMPER.replace("length = 1.0", f"length = 1.0\nstep = {coarse!r}"))


def test_a_duration_longer_than_the_scenes_is_bounded_too():
    """The scene file is checked at its own duration; --duration 3600 at a step of 0.5 ms would
    be 7.2 million samples a mode, found before any is computed."""
    text = DAMPER.replace("length = 1.0", "length = 1.0\nstep = 0.0005")
    error = the_error(text, duration=3600.0, spec="damper-press")
    at_line_of(error, text, "step = 0.0005")
    assert "over the 3600 s animated" in error.message


def test_a_damper_keeps_only_the_motion_it_may_read():
    """Each mode is integrated to the horizon; what a later mode replaces is let go, so that a
    scene of many modes holds about one horizon of samples, not one per mode."""
    spec = parse_scene(DAMPER).actors[0]
    actor = spec.make(10.0)
    for k in range(8):
        actor.enter(spec.modes["Pressed" if k % 2 else "Released"], float(k))
    kept = sum(len(s.values) for s in actor.motion.items)
    assert kept <= 10.0 / actor.step + 3 * len(actor.motion.items)


def test_a_box_too_small_to_represent_turns_without_torque():
    text = re.sub(r"size = \[[^\]]*\]", "size = [1e-300, 1e-300, 1e-300]", BOX)
    text = re.sub(r"torque = \[[^\]]*\]", "torque = [0, 0, 0]", text)
    assert "1e-300" in text
    play = plan_scene(system("tumbling-box"), parse_scene(text), 2.0, 5)
    assert play.stage.frames == 10


def test_a_torque_that_spins_a_light_box_past_any_speed_is_an_error_at_the_torque():
    text = BOX.replace("mass = ", "mass = 1e-300 #")
    error = the_error(text)
    at_line_of(error, text, "torque =")
    assert "faster than 1e+12 rad/s" in error.message


def test_a_needle_is_an_error_at_its_size():
    text = re.sub(r"size = \[[^\]]*\]", "size = [1e-12, 1e-12, 1]", BOX)
    error = the_error(text)
    at_line_of(error, text, "size =")


def test_a_rotation_step_too_fine_is_an_error_at_the_step():
    text = re.sub(r"step = \S+", "step = 1e-12", BOX)
    error = the_error(text)
    at_line_of(error, text, "step = 1e-12")
    assert "Runge–Kutta steps" in error.message and "use step = " in error.hint


@pytest.mark.parametrize("old, new, key", [
    ("clearance = 0.3", "clearance = 0.3\nresolution = 0.0001", "resolution = 0.0001"),
    ("region = [-0.6, -1.6, 4.8, 1.4]", "region = [-100, -100, 100, 100]", "region = [-100"),
])
def test_a_path_grid_too_large_is_an_error_with_a_resolution_that_fits(old, new, key):
    text = PATH.replace(old, new)
    error = the_error(text, str(ROOT / "scenes/biped-path.toml"))
    at_line_of(error, text, key)
    coarse = hinted(error, r"use resolution = (\S+) or more")
    values = dict(parse_scene(PATH, str(ROOT / "scenes/biped-path.toml")).actors[0].values)
    values.update(parse_scene(text.replace(new, old), str(ROOT / "scenes/biped-path.toml")).actors[0].values)
    region = [-100, -100, 100, 100] if "region" in key else values["region"]
    actor = KINDS["path"]("route", {**values, "region": region, "resolution": coarse}, 10.0)
    assert actor.size_problem() is None  # the hint fits (without solving 140,000 points here)


# ---------------------------------------------------------------- every kind at its range ends

RANGE_ENDS = """
import sys
sys.path.insert(0, {tests!r})
from test_scenes_bounds import range_ends
range_ends({scene!r}, {heavy!r})
"""


def range_ends(scene_name: str, heavy: bool) -> None:
    """Each numeric key of each actor of a shipped scene (and of its modes) at each end of its
    range, the scene run for its duration (2 s in `make test`): it runs or is a SpecError, within 2 GB; prints the
    cases that were neither, and exits 1 if there were any."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
    path = ROOT / "scenes" / f"{scene_name}.toml"
    spec = system(scene_name)
    failures = []
    for what, text in _range_end_scenes(path.read_text(), heavy):
        try:
            plan_scene(spec, parse_scene(text, str(path)), None if heavy else 2.0, 5)
        except SpecError:
            pass
        except BaseException as exc:  # noqa: BLE001  (MemoryError, a crash: what the test is for)
            failures.append(f"{what}: {type(exc).__name__}: {exc}")
    print("\n".join(failures))
    sys.exit(1 if failures else 0)


def _range_end_scenes(text: str, heavy: bool):
    import tomllib

    data = tomllib.loads(text)
    for name, actor in data.get("actors", {}).items():
        kind = KINDS[actor["kind"]]
        for key, param in kind.params.items():
            for value in _ends(param, heavy):
                yield (name, key, value), _set_key(text, ("actors", name), key, value)
        modes = list(actor.get("modes", {}).items())
        for activity, mode in modes if heavy else modes[:2]:  # `make test`: the first two modes
            for key, param in kind.mode_params.items():
                if key in mode or param.default is not None:
                    for value in _ends(param, heavy):
                        yield (name, activity, key, value), _set_key(text, ("actors", name, "modes", activity),
                                                                     key, value)


def _ends(param, heavy: bool) -> list[str]:
    """The ends of a key's range as TOML values; an open lower end 0 as the least numbers above it."""
    bounds = param.bounds
    least = [1e-300, 1e-100, 1e-12] if heavy else [1e-300, 1e-12]
    lows = least if bounds.open_low and bounds.low == 0 else [bounds.low]
    values = [v for v in lows + [bounds.high] if v in bounds]
    return [repr(v) if param.size is None else "[" + ", ".join([repr(v)] * param.size) + "]" for v in values]


def _set_key(text: str, table: tuple[str, ...], key: str, value: str) -> str:
    lines = text.splitlines()
    header = "[" + ".".join(table) + "]"
    start = next(i for i, line in enumerate(lines) if line.split("#")[0].strip() == header)
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    body = [line for line in lines[start + 1:end] if not re.match(r"\s*%s\s*=" % re.escape(key), line)]
    return "\n".join(lines[:start + 1] + [f"{key} = {value}"] + body + lines[end:]) + "\n"


@pytest.mark.parametrize("scene", sorted(p.stem for p in (ROOT / "scenes").glob("*.toml")))
def test_every_kinds_keys_at_their_range_ends_run_or_are_errors(scene):
    run = subprocess.run([sys.executable, "-c", RANGE_ENDS.format(tests=str(Path(__file__).parent),
                                                                  scene=scene, heavy=HEAVY)],
                         capture_output=True, text=True, cwd=ROOT, timeout=1200)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]


# ---------------------------------------------------------------- modes that end too often

PENDULUM = (ROOT / "scenes/pendulum-clock.toml").read_text()


def test_a_pendulum_too_short_is_an_error_at_its_length_with_one_that_fits():
    """A string of 1e-100 m swings 3 million times a second: each swing is a step of the timed
    run, which would not end."""
    text = PENDULUM.replace("length = 3.0", "length = 1e-100").replace("radius = 1.0", "radius = 1e-12")
    error = the_error(text)
    at_line_of(error, text, "length = 1e-100")
    assert "swings that end a mode" in error.message
    enough = hinted(error, r"a length of at least (\S+) m")
    fits = parse_scene(text.replace("length = 1e-100", f"length = {enough!r}"))
    if HEAVY:  # the estimate is the run's: 20,000 events at 0.5 ms each
        assert 15_000 < len(plan_scene(system("pendulum-clock"), fits, None, 5).events) < 20_000


def test_an_actor_whose_events_fire_too_often_stops_the_run_at_the_event(monkeypatch):
    import esm.actors.stage

    monkeypatch.setattr(esm.actors.stage, "MAX_ACTOR_EVENTS", 10)
    error = the_error(PENDULUM, duration=60.0, spec="pendulum-clock")
    assert "fired its modes' events 10 times" in error.message
    lines = PENDULUM.splitlines()
    assert lines[error.pos.line - 1].startswith("event = ")
