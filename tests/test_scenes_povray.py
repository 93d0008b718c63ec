"""Scenes ray-traced by POV-Ray with names POV-Ray cannot read: an actor's name (a quoted TOML key)
is any string, so it is mangled into an identifier of its own, and text written into the SDL
(comments) cannot end its line early (docs/scenes.md)."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import esm
from esm.actors.scenefile import parse_scene
from esm.actors.shapes import BALL, Part
from esm.actors.stage import Stage, plan_scene
from esm.drawing.povray import PovrayRenderer, frame_text, part_identifiers, scene_text, sdl_comment

ROOT = Path(__file__).resolve().parent.parent
needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason="POV-Ray (Debian's povray) not installed")

# Each would, pasted into `#declare NAME_bob = …`, run POV-Ray's file directives.
HOSTILE = [
    'X = 1;\n#fopen F "pwned.txt" write #write (F, "owned") #fclose F\n#declare Y',
    'a = 0; #fopen G "pwned2.txt" write #write (G, "x") #fclose G #declare b',
    'q // comment\n#fopen H "pwned3.txt" write #fclose H\n#declare r',
    '"\\\n#fopen K "pwned4.txt" write #fclose K //',
]
ORDINARY = ["my pendulum", "x-y", "x_y", "x y", "1", "pêndulo", "sphere", "I", "CameraX", "Violated", "x",
            "pi", "clock", "end", "", "ü" * 80]


def pendulum_scene(names: list[str]) -> str:
    """A scene of one pendulum per name (the first times the machine's events), side by side."""
    text = 'name = "names"\n'
    for k, name in enumerate(names):
        key = json.dumps(name)  # a TOML basic string key: the name as given
        text += (f'[actors.{key}]\nkind = "pendulum"\nmachine = "PENDULUM"\namplitude = 20\nphase = 180\n'
                 f"length = 0.5\nradius = 0.2\npivot = [{2 * k}, 1, 0]\n")
        if k == 0:
            text += f'[actors.{key}.modes.ToRight]\nuntil = "right"\nevent = "reach_right"\n'
    return text


def stage_of(names: list[str]) -> Stage:
    scene = parse_scene(pendulum_scene(names), "names.toml")
    assert [a.name for a in scene.actors] == names
    play = plan_scene(esm.load(ROOT / "specs/pendulum-clock.esm").system(), scene, 0.2, 10)
    return play.stage


def declared(inc: str) -> list[str]:
    return re.findall(r"^#declare (\S+) =", inc, re.M)


def test_identifiers_are_povray_identifiers_unique_and_not_reserved():
    names = HOSTILE + ORDINARY
    stage = stage_of(names)
    idents = part_identifiers(stage.parts)
    assert len(idents) == len(stage.parts) == len(set(idents))
    for ident in idents:
        # a letter first, then letters, digits and `_`; an upper-case letter, since every word
        # POV-Ray reserves is lower-case; not one of the scene file's own names
        assert re.fullmatch(r"[A-Z][A-Za-z0-9_]*", ident) and ident not in ("CameraX", "Violated", "I")
    assert part_identifiers(stage.parts) == idents  # the same in the scene and every frame


def test_names_that_mangle_alike_stay_distinct():
    stage = stage_of(["x-y", "x_y", "x y", "x.y"])
    inc = frame_text(stage, 0)
    bobs = [d for d in declared(inc) if d.endswith("bob") or "bob_" in d]
    assert len(bobs) == 4 == len(set(bobs))
    # every declared part is drawn by the scene, each from its own array
    scene = scene_text(stage, (32, 24))
    for ident in declared(inc)[1:]:
        assert f"{ident}[" in scene


def test_a_comment_holds_one_line_of_printable_text():
    for text in ['a\nb', 'a\r#fopen', 'a\u2028b', 'x\x00y', 'pêndulo', "\\"]:
        comment = sdl_comment(text)
        assert "\n" not in comment and "\r" not in comment
        assert comment.isascii() and comment.isprintable()


def test_frame_and_scene_text_quote_no_name():
    stage = stage_of(HOSTILE)
    for text in (scene_text(stage, (32, 24)), frame_text(stage, 0)):
        for line in text.splitlines():
            assert "#fopen" not in line or line.startswith("//"), line
            assert "#write" not in line or line.startswith("//"), line


@needs_povray
def test_hostile_names_render_and_povray_writes_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    stage = stage_of(HOSTILE)
    folder = tmp_path / "pov"
    with PovrayRenderer(stage, (32, 24), keep=folder, antialias=None, quality=2) as pov:
        frame = pov.render(0)
    assert frame.shape == (24, 32, 4)
    written = {p.name for p in tmp_path.rglob("*")} - {"pov"}
    assert not [n for n in written if "pwned" in n], written
    assert {n for n in written if not n.startswith("frame")} == {"scene.pov"}


@needs_povray
def test_ordinary_names_render(tmp_path):
    stage = stage_of(ORDINARY)
    with PovrayRenderer(stage, (32, 24), keep=tmp_path, antialias=None, quality=2) as pov:
        frame = pov.render(0)
    assert frame.shape == (24, 32, 4) and frame[..., :3].std() > 5


@needs_povray
def test_a_part_name_with_a_newline_renders(tmp_path):
    points = np.zeros((1, 1, 3)) + [0, 1, 0]
    stage = Stage(np.zeros(1), [Part("a\nb", BALL, "glass", 0.3, points), Part("a b", BALL, "metal", 0.2, points + 1)],
                  ["caption\n#fopen"], np.zeros(1, bool), "", "title\n#fopen F")
    with PovrayRenderer(stage, (32, 24), keep=tmp_path, antialias=None, quality=2) as pov:
        assert pov.render(0).shape == (24, 32, 4)


@needs_povray
def test_a_point_that_overflowed_renders_out_of_the_picture(tmp_path):
    points = np.array([[[0.0, 1.0, 0.0], [np.inf, 1.0, 0.0], [np.nan, -np.inf, 1e300]]])
    stage = Stage(np.zeros(1), [Part("rod", "polyline", "metal", 0.05, points),
                                Part("ball", BALL, "glass", 0.3, points[:, :1])], [""], np.zeros(1, bool))
    assert "inf" not in frame_text(stage, 0) and "nan" not in frame_text(stage, 0)
    with PovrayRenderer(stage, (32, 24), keep=tmp_path, antialias=None, quality=2) as pov:
        assert pov.render(0).shape == (24, 32, 4)
