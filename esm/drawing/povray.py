"""Shaded frames of a play by POV-Ray, as the seed makes them (2.1, 9.1.4): one fixed scene file
(`scene.pov`: camera, lights, floor, and every part built from declared data) and one data file
per frame (`frameNNNNN.inc`: the `#declare`s of that frame), which `povray` reads as an include
header (+HI, the seed's `copy frameN.h frame.h`) and ray-traces to a PNG.

World axes are right-handed with z towards the viewer; POV-Ray's are left-handed with z into the
picture, so z changes sign on the way out.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import unicodedata
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..actors.shapes import BALL, BOX, POLYLINE, Part
from ..actors.stage import Stage
from ..base.errors import InputError

__all__ = ["find_povray", "PovrayRenderer", "scene_text", "frame_text", "TEXTURES", "part_identifiers",
           "sdl_comment"]

TEXTURES = {
    "metal": "pigment { color rgb <0.55, 0.58, 0.62> } finish { metallic specular 0.6 roughness 0.02 reflection 0.25 }",
    "glass": "pigment { color rgbf <0.75, 0.88, 1.0, 0.75> } finish { specular 0.8 roughness 0.005 reflection 0.1 } "
             "interior { ior 1.5 }",
    "body": "pigment { color rgb <0.22, 0.23, 0.26> } finish { specular 0.4 roughness 0.03 }",
    "spring": "pigment { color rgb <0.72, 0.40, 0.16> } finish { metallic specular 0.5 reflection 0.15 }",
    "frame": "pigment { color rgb <0.75, 0.77, 0.80> } finish { metallic specular 0.5 reflection 0.2 }",
}
LOOKAHEAD = 4  # frames handed to POV-Ray ahead of the one asked for
# The scene file's own identifiers, which no part may take (`I` counts a polyline's points).
OWN_IDENTIFIERS = frozenset({"CameraX", "Violated", "I"})
IDENTIFIER_LENGTH = 40  # of the name's part of an identifier; longer names are cut (and numbered)
_NOT_IDENTIFIER = re.compile(r"[^A-Za-z0-9_]")


def part_identifiers(parts: list[Part]) -> list[str]:
    """A POV-Ray identifier for each part, in order: `P_` then the part's name with accents
    dropped and every other character that an identifier cannot hold made `_`, numbered
    (`_2`, `_3`, …) when it would equal an earlier one. A part's name comes from the scene file
    (an actor's name is any string), so it is never pasted into the SDL itself. The prefix starts
    with a capital letter, and every word POV-Ray reserves is lower-case."""
    taken = set(OWN_IDENTIFIERS)
    out = []
    for part in parts:
        plain = unicodedata.normalize("NFKD", part.name).encode("ascii", "ignore").decode("ascii")
        base = "P_" + _NOT_IDENTIFIER.sub("_", plain)[:IDENTIFIER_LENGTH]
        ident, number = base, 1
        while ident in taken:
            number += 1
            ident = f"{base}_{number}"
        taken.add(ident)
        out.append(ident)
    return out


def sdl_comment(text: str) -> str:
    """`text` as the body of a `//` comment: one line of printable ASCII, since a line break of
    any kind would end the comment and let the rest be read as SDL."""
    ascii_text = text.encode("ascii", "backslashreplace").decode("ascii")
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in ascii_text)


def find_povray() -> str:
    """The path of `povray`, or an InputError (exit 2) saying which package to install."""
    found = shutil.which("povray")
    if found is None:
        raise InputError("--renderer povray needs POV-Ray, and `povray` is not on PATH: install "
                         "Debian's package `povray` (sudo apt-get install povray; tools/setup does "
                         "it), or use the default stick renderer")
    return found


FAR = 1e9  # metres: where a coordinate that overflowed (a spring of 1e-300 N/m pushed) is drawn


def _vec(p) -> str:
    """A world point as a POV-Ray vector; SDL has no `inf` or `nan`, so an overflowed coordinate
    is drawn FAR away (out of the picture) and an undefined one at 0."""
    x, y, z = np.nan_to_num(np.asarray(p, dtype=float), nan=0.0, posinf=FAR, neginf=-FAR).clip(-FAR, FAR)
    return f"<{x:.5f}, {y:.5f}, {-z:.5f}>"


def _camera(stage: Stage) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the camera looks at, where it stands, and how big the scene is."""
    shift = np.zeros((stage.frames, 1, 3))
    if stage.camera_x is not None:  # the extent as the camera that follows the body sees it
        shift[:, 0, 0] = stage.camera_x
    pts = np.concatenate([(_frame_points(p) - shift).reshape(-1, 3) for p in stage.parts] + [np.zeros((1, 3))])
    pts = pts[np.isfinite(pts).all(axis=1)]
    low, high = pts.min(axis=0), pts.max(axis=0)
    centre = (low + high) / 2
    size = float(max(high[0] - low[0], high[1] - low[1], 0.5))
    # The seed's view of the pendulum (camera <2, 4, −8> at <0, 3, 0>), scaled to the scene.
    eye = centre + size * np.array([0.3, 0.3, 2.2])
    return centre, eye, size


def _frame_points(part: Part) -> np.ndarray:
    """The points that bound a part at each frame, (frames, k, 3): a box's corners, not its axes."""
    if part.shape == BOX:
        return np.stack([part.corners(f) for f in range(part.points.shape[0])])
    return part.points


def scene_text(stage: Stage, size: tuple[int, int]) -> str:
    """The fixed scene file: it draws every part from the arrays a frame's include declares."""
    centre, eye, extent = _camera(stage)
    width, height = size
    idents = part_identifiers(stage.parts)
    lines = [f"// esm: {sdl_comment(stage.title)}, the fixed scene; each frame's data comes from "
             "frameNNNNN.inc (+HI)",
             "#version 3.7;",
             "global_settings { assumed_gamma 1.0 }",
             "#ifndef (CameraX) #declare CameraX = 0; #end",
             f"camera {{ location {_vec(eye)} + CameraX * x look_at {_vec(centre)} + CameraX * x "
             f"right x*{width / height:.5f} angle 48 }}",
             f"light_source {{ {_vec(centre + extent * np.array([0.8, 1.4, 0.2]))} + CameraX * x color rgb 0.8 }}",
             f"light_source {{ {_vec(centre + extent * np.array([-0.8, 1.4, 0.2]))} + CameraX * x color rgb 0.6 }}",
             "#ifndef (Violated) #declare Violated = 0; #end",
             "background { color rgb (Violated ? <0.96, 0.71, 0.71> : <0.53, 0.81, 0.92>) }",
             "plane { y, 0 pigment { checker color rgb <0.80, 0.25, 0.2> color rgb <0.95, 0.85, 0.3> "
             f"scale {max(extent / 6, 0.1):.4f} }} finish {{ diffuse 0.8 }} }}"]
    for part, name in zip(stage.parts, idents):
        texture = TEXTURES.get(part.style, TEXTURES["body"])
        lines.append(f"// {name}: {sdl_comment(part.name)}")
        if part.shape == BALL:
            lines.append(f"sphere {{ {name}[0], {part.radius:.5f} {texture} }}")
        elif part.shape == BOX:
            lines.append(f"box {{ <-1, -1, -1>, <1, 1, 1> matrix <{name}[1].x, {name}[1].y, {name}[1].z, "
                         f"{name}[2].x, {name}[2].y, {name}[2].z, {name}[3].x, {name}[3].y, {name}[3].z, "
                         f"{name}[0].x, {name}[0].y, {name}[0].z> {texture} }}")
        elif part.shape == POLYLINE:
            r = max(part.radius, 0.005)
            count = part.points.shape[1]
            lines.append(f"union {{ #local I = 0; #while (I < {count - 1}) "
                         f"cylinder {{ {name}[I], {name}[I + 1], {r:.5f} }} sphere {{ {name}[I + 1], {r:.5f} }} "
                         f"#local I = I + 1; #end sphere {{ {name}[0], {r:.5f} }} {texture} }}")
    return "\n".join(lines) + "\n"


def frame_text(stage: Stage, index: int) -> str:
    """One frame's data file, as the seed's FRAME.H: a `#declare` per moving part."""
    lines = [f"// esm: frame {index}, t = {stage.times[index]:.4f} s",
             f"#declare Violated = {1 if stage.violated[index] else 0};"]
    if stage.camera_x is not None:
        lines.append(f"#declare CameraX = {float(stage.camera_x[index]):.5f};")
    for part, name in zip(stage.parts, part_identifiers(stage.parts)):
        pts = part.points[index]
        lines.append(f"#declare {name} = array[{len(pts)}] {{{', '.join(_vec(p) for p in pts)}}};")
    return "\n".join(lines) + "\n"


class PovrayRenderer:
    """Renders frame `i` of a stage with POV-Ray into an RGBA array (the clock and caption drawn
    over it). Use it as a context manager: it owns the folder of .pov/.inc/.png files, which is
    `keep` (kept) if given, else a temporary one (removed)."""

    def __init__(self, stage: Stage, size: tuple[int, int] = (640, 480), keep: str | os.PathLike | None = None,
                 quality: int = 9, antialias: float | None = 0.3):
        self.stage = stage
        self.size = size
        self.povray = find_povray()
        self._temp = None if keep else tempfile.TemporaryDirectory(prefix="esm-povray-")
        self.folder = Path(keep) if keep else Path(self._temp.name)  # type: ignore[union-attr]
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / "scene.pov").write_text(scene_text(stage, size))
        self.options = [f"+W{size[0]}", f"+H{size[1]}", f"+Q{quality}", "-D", "-V", "-GA", "+FN", "+WT1"]
        if antialias:
            self.options.append(f"+A{antialias}")
        self._pool = ThreadPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1)))
        self._jobs: dict[int, Future] = {}

    def __enter__(self) -> "PovrayRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
        if self._temp is not None:
            self._temp.cleanup()

    def _trace(self, index: int) -> Path:
        inc = self.folder / f"frame{index:05d}.inc"
        png = self.folder / f"frame{index:05d}.png"
        inc.write_text(frame_text(self.stage, index))
        run = subprocess.run([self.povray, f"+HI{inc.name}", "+Iscene.pov", f"+O{png.name}", *self.options],
                             cwd=self.folder, capture_output=True, text=True)
        if run.returncode != 0 or not png.exists():
            detail = (run.stderr or run.stdout).strip().splitlines()[-3:]
            raise InputError(f"povray could not render frame {index} (exit {run.returncode}): "
                             + " / ".join(detail))
        return png

    def render(self, i: int) -> np.ndarray:
        """Frame `i` as an (height, width, 4) uint8 array."""
        import imageio.v3 as iio

        for k in range(i, min(i + LOOKAHEAD, self.stage.frames)):
            if k not in self._jobs:
                self._jobs[k] = self._pool.submit(self._trace, k)
        png = self._jobs.pop(i).result()
        rgb = iio.imread(png)[..., :3]
        if self._temp is not None:
            png.unlink(missing_ok=True)
        return self._overlay(rgb, i)

    def _overlay(self, rgb: np.ndarray, i: int) -> np.ndarray:
        from PIL import Image, ImageDraw

        image = Image.fromarray(np.ascontiguousarray(rgb)).convert("RGBA")
        draw = ImageDraw.Draw(image)
        font = self._font()
        text = f"t = {self.stage.times[i]:5.2f} s   {self.stage.captions[i]}"
        draw.multiline_text((8, 6), text, fill=(0, 0, 0, 255), font=font)
        if self.stage.violated[i] and self.stage.violation_text:
            draw.text((8, self.size[1] - 22), self.stage.violation_text, fill=(176, 0, 0, 255), font=font)
        return np.asarray(image)

    def _font(self):
        """matplotlib's DejaVu Sans Mono (the stick frames' font), sized to the frame."""
        if not hasattr(self, "_cached_font"):
            from matplotlib import font_manager
            from PIL import ImageFont

            size = max(9, round(12 * min(self.size[0] / 640, self.size[1] / 480)))
            self._cached_font = ImageFont.truetype(font_manager.findfont("DejaVu Sans Mono"), size)
        return self._cached_font
